//! `frw diagnose`: the sim-to-real gap, printed, plotted and logged.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use frw_diagnosis::diagnose::candidates::Effect;
use frw_diagnosis::diagnose::{Diagnosis, Options, RoadSource};
use frw_diagnosis::measurement::{Role, RunPrep};
use frw_diagnosis::plan::NextTest;
use frw_ops::diagnose::{DiagnoseRequest, Measured};

use crate::plot::{Frame, Series, bars, heatmap, intervals, svg};

/// The arguments of `frw diagnose`.
#[derive(Debug, clap::Args)]
pub struct DiagnoseArgs {
    /// The nominal model (scenario TOML) [default: the measurement description's
    /// `scenario`].
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Measured run to fit on, in the ideal layout (CSV or MCAP, docs/model.md "Measured
    /// runs").
    #[arg(
        long,
        required_unless_present = "measurement",
        conflicts_with = "measurement"
    )]
    pub fit: Option<PathBuf>,
    /// Held-out measured run [default: the fit run's last 40 %].
    #[arg(long, conflicts_with = "measurement")]
    pub holdout: Option<PathBuf>,
    /// A measurement description (TOML): a ride test's logger files, sensors, speed
    /// source and course profile, fit and held-out runs (docs/ride-test-data.md).
    #[arg(long)]
    pub measurement: Option<PathBuf>,
    /// Write the gap map, PSD overlays, windows, candidates and fingerprint here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Where to write the corrected scenario.
    #[arg(long, default_value = frw_ops::diagnose::CORRECTED)]
    pub corrected: PathBuf,
    /// Try only these candidates (comma-separated names).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Lowest 1/3-octave band centre (Hz).
    #[arg(long, default_value_t = Options::default().f_low)]
    pub f_low: f64,
    /// Highest 1/3-octave band centre (Hz) [default: 50, or the highest the data's
    /// sample rate allows].
    #[arg(long)]
    pub f_high: Option<f64>,
    /// Least relative held-out improvement that counts as evidence.
    #[arg(long, default_value_t = Options::default().threshold)]
    pub threshold: f64,
    /// Where the road comes from: `measured` (the run's road channel or course, and
    /// estimated from the vehicle's channels where it has neither) or `estimate` (always
    /// estimated, and a measured road compared with the estimate).
    #[arg(long, value_enum, default_value_t = RoadArg::Measured)]
    pub road: RoadArg,
    /// Write the held-out run, measured and as the nominal, recalibrated and corrected
    /// models predict it, and the residual, as an MCAP log for Foxglove (with the
    /// layout beside it).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Encoding of the `--log` messages.
    #[arg(long, value_enum, default_value_t = crate::LogEncoding::library_default(), requires = "log")]
    pub encoding: crate::LogEncoding,
    /// A plan file (TOML, its `[plan]` the conditions a next test may vary: classes,
    /// speeds, obstacles, channels, duration): rank every candidate test by how far it
    /// sets the leading hypotheses apart, and write the best as a scenario and a
    /// measurement plan beside the corrected scenario (docs/diagnosis.md "The next test")
    #[arg(long)]
    pub plan: Option<PathBuf>,
}

/// `--road`: where the road comes from.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum RoadArg {
    /// The run's road channel or course; estimated where it has neither.
    Measured,
    /// Estimated from the vehicle's own channels.
    Estimate,
}

/// Runs `frw diagnose`: the request from the arguments, the diagnosis by the library,
/// then the report rendered (text, `--json`, HTML) beside the files it wrote.
pub fn run(a: DiagnoseArgs, json_out: bool) -> Result<()> {
    let measured = match (a.measurement, a.fit) {
        (Some(m), _) => Measured::Description(m),
        (None, Some(fit)) => Measured::Runs {
            fit,
            holdout: a.holdout,
        },
        (None, None) => unreachable!("clap requires --fit without --measurement"),
    };
    let spinning = match measured {
        Measured::Description(_) => "aligning the runs and diagnosing",
        Measured::Runs { .. } => "diagnosing (fitting every candidate)",
    };
    let req = DiagnoseRequest {
        model: a.model,
        measured,
        options: Options {
            f_low: a.f_low,
            f_high: a.f_high,
            threshold: a.threshold,
            road: match a.road {
                RoadArg::Measured => RoadSource::Measured,
                RoadArg::Estimate => RoadSource::Estimate,
            },
            only: a
                .only
                .iter()
                .map(|n| Effect::named(n))
                .collect::<frw_diagnosis::Result<_>>()?,
            ..Options::default()
        },
        corrected: a.corrected,
        log: a.log,
        encoding: a.encoding.encoding(),
        plan: a.plan.as_deref().map(frw_io::plan_file::load).transpose()?,
    };
    let spinner = crate::progress::spinner(spinning);
    let done = frw_ops::diagnose::diagnose(&req)?;
    if let Some(s) = spinner {
        s.finish_and_clear();
    }
    let d = &done.diagnosis;
    let index = a
        .report
        .as_deref()
        .map(|dir| write_report(dir, d, done.next_test.as_ref().map(|n| &n.0)))
        .transpose()?;
    if json_out {
        println!("{}", serde_json::to_value(done.report(index))?);
        return Ok(());
    }
    if let Some(p) = &done.measurement {
        print!("{}", measurement_summary(p));
    }
    print!("{}", summary(d));
    println!("corrected scenario: {}", done.corrected.display());
    for p in &done.road_files {
        println!(
            "estimated road: {} (x, z, z_sd in m; frw run takes it as road.profile)",
            p.display()
        );
    }
    if let Some(p) = index {
        println!("report: {}", p.display());
    }
    if let (Some(p), Some(l)) = (&done.log, &done.layout) {
        println!(
            "log: {} (the held-out run: /measured, /nominal, /recalibrated, /corrected, /residual)",
            p.display()
        );
        println!("layout: {} (its Diagnosis tab overlays them)", l.display());
    }
    if let Some((nt, scenario, plan)) = &done.next_test {
        print!("{}", next_test_table(nt));
        println!(
            "next test: {} (scenario), {} (measurement plan)",
            scenario.display(),
            plan.display()
        );
    }
    println!("{} simulations in {:.1} s", d.simulations, done.seconds);
    Ok(())
}

/// The next test's ranking as a table.
pub fn next_test_table(nt: &NextTest) -> String {
    let mut s = format!(
        "\nNext test: telling {} apart{}\n  rank  class  speed m/s  obstacle m  channels added         separation  best channel   rehearsal (each hypothesis's twin diagnosed as)\n",
        nt.hypotheses.join(" from "),
        if nt.needed {
            ""
        } else {
            " (the runs so far already separate them)"
        }
    );
    for (i, r) in nt.ranking.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {:>4}  {:<5}  {:>9.1}  {:>10}  {:<21}  {:>10.3}  {:<13}  {}",
            i + 1,
            format!("{:?}", r.class),
            r.speed,
            r.obstacle.map_or("-".to_string(), |h| format!("{h:.3}")),
            if r.added.is_empty() {
                "-".to_string()
            } else {
                r.added.join(",")
            },
            r.separation,
            r.best_channel,
            r.rehearsal.as_ref().map_or("-".to_string(), |h| {
                let said: Vec<String> = h
                    .said
                    .iter()
                    .map(|s| format!("{} → {} {:.2}", s.hypothesis, s.diagnosed, s.weight))
                    .collect();
                format!(
                    "{}: {}",
                    if h.settled {
                        "settles"
                    } else {
                        "does not settle"
                    },
                    said.join("; ")
                )
            })
        );
    }
    s
}

/// How each run of a measurement description was placed and cut.
pub fn measurement_summary(runs: &[RunPrep]) -> String {
    let mut s = String::from("Runs (measurement description)\n");
    let _ = writeln!(
        s,
        "  {:<10} {:<8} {:>10} {:>6} {:>17} {:>9}  segments used",
        "run", "role", "start (m)", "corr", "speed (m/s)", "rate (Hz)"
    );
    for r in runs {
        let _ = writeln!(
            s,
            "  {:<10} {:<8} {:>10.3} {:>6} {:>5.2} [{:.2}–{:.2}] {:>9.0}  {}",
            r.name,
            match r.role {
                Role::Fit => "fit",
                Role::Holdout => "holdout",
            },
            r.start,
            r.correlation.map_or("given".into(), |c| format!("{c:.2}")),
            r.speed[0],
            r.speed[1],
            r.speed[2],
            r.rates[0],
            r.segments
                .iter()
                .map(|w| format!("{:.1}–{:.1} s", w[0], w[1]))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if let Some(f) = r.first_start {
            let _ = writeln!(
                s,
                "             start {f:.3} m by the nominal model, moved by the chosen one"
            );
        }
        for d in &r.dropouts {
            let _ = writeln!(s, "             dropout {:.2}–{:.2} s", d[0], d[1]);
        }
        for n in &r.notes {
            let _ = writeln!(s, "             {n}");
        }
    }
    s.push('\n');
    s
}

/// The readable summary of the three answers.
pub fn summary(d: &Diagnosis) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "fit run   {} (scored {:.1}–{:.1} s)\nheld out  {} (scored {:.1}–{:.1} s){}\n",
        d.fit_run,
        d.windows[0][0],
        d.windows[0][1],
        d.holdout_run,
        d.windows[1][0],
        d.windows[1][1],
        if d.split {
            "  [one run split in time]"
        } else {
            ""
        }
    );
    let g = &d.gap_holdout;
    let _ = writeln!(
        s,
        "1. Where the gap lies (nominal model, held-out run; cost = mean NMSE {:.4})",
        g.cost
    );
    let _ = writeln!(
        s,
        "  {:<12} {:>7} {:>7} {:>7} {:>7} {:>7} {:>15} {:>7} {:>6}",
        "channel", "NRMSE", "fit %", "SG M", "SG P", "U1", "bias/var/cov", "LSD dB", "share"
    );
    for c in &g.channels {
        let _ = writeln!(
            s,
            "  {:<12} {:>7.3} {:>7.1} {:>+7.3} {:>7.3} {:>7.3}  {:>4.2}/{:>4.2}/{:>4.2} {:>7.2} {:>5.1}%",
            c.channel,
            c.nrmse,
            c.fit_percent,
            c.sg_magnitude,
            c.sg_phase,
            c.theil_u1,
            c.theil_bias,
            c.theil_variance,
            c.theil_covariance,
            c.log_spectral_distance_db,
            100.0 * c.share
        );
    }
    let _ = writeln!(
        s,
        "  cells carrying most of the gap (channel @ 1/3-octave band):"
    );
    for b in g.top_cells.iter().take(5) {
        let _ = writeln!(
            s,
            "    {:<12} @ {:>5} Hz  {:>5.1} % of the gap, measured − model {:+.1} dB{}",
            b.channel,
            frw_core::spectra::nominal_center(b.center),
            100.0 * b.share,
            b.diff_db,
            if b.significant { ", road-coherent" } else { "" }
        );
    }
    let st = &g.stations;
    let _ = writeln!(
        s,
        "  by station: hull {:.0} %, 1: {:.0} %, 2: {:.0} %, 3: {:.0} %, 4: {:.0} %, 5: {:.0} %",
        100.0 * st[0],
        100.0 * st[1],
        100.0 * st[2],
        100.0 * st[3],
        100.0 * st[4],
        100.0 * st[5]
    );
    for c in &g.conditions {
        let _ = writeln!(
            s,
            "  while {:<42} {:>5.1} % of the time, {:>5.1} % of the gap (×{:.2})",
            c.name,
            100.0 * c.time_share,
            100.0 * c.gap_share,
            c.lift
        );
    }
    if g.windows.is_empty() {
        let _ = writeln!(
            s,
            "  no 2-s window carries over twice the mean residual energy"
        );
    }
    for w in g.windows.iter().take(3) {
        let _ = writeln!(
            s,
            "  window {:.1}–{:.1} s: ×{:.1} the mean residual energy ({:.1} % of it)",
            w.start,
            w.end,
            w.ratio,
            100.0 * w.share
        );
    }
    let _ = writeln!(
        s,
        "\n2. Which unmodelled effect (fitted on the fit run, judged on the held-out run)"
    );
    let _ = writeln!(
        s,
        "  {:<34} {:>6} {:>10} {:>10} {:>8}",
        "candidate", "params", "fit cost", "held-out", "gain"
    );
    for c in &d.candidates {
        let _ = writeln!(
            s,
            "  {:<34} {:>6} {:>10.5} {:>10.5} {:>+7.1}%",
            c.name,
            c.extra_params,
            c.fit_cost,
            c.holdout_cost,
            100.0 * c.gain
        );
    }
    let v = &d.verdict;
    let _ = writeln!(
        s,
        "  verdict: {}{} — {} (confidence {:.2}, margin over the runner-up {:.1} %{})",
        v.kind.name().to_uppercase(),
        if v.effects.is_empty() {
            String::new()
        } else {
            format!(" {}", v.effects.join(" + "))
        },
        v.message,
        v.confidence,
        100.0 * v.margin,
        if v.low_confidence {
            ", LOW CONFIDENCE"
        } else {
            ""
        }
    );
    let weights: Vec<String> = v
        .weights
        .iter()
        .filter(|w| w.weight > 0.0)
        .map(|w| format!("{} {:.2}", w.hypothesis, w.weight))
        .collect();
    let _ = writeln!(
        s,
        "  weights (held-out bootstrap): {}",
        if weights.is_empty() {
            "-".to_string()
        } else {
            weights.join(", ")
        }
    );
    for u in &v.unfit {
        let _ = writeln!(
            s,
            "  not fitted: {:<12} NMSE {:.4} (noise floor {:.4}), {:.0} % of it at {} Hz — {}",
            u.channel,
            u.nmse,
            u.floor,
            100.0 * u.band_share,
            u.band,
            u.description
        );
    }
    for f in &v.sensor_faults {
        let _ = writeln!(
            s,
            "  sensor fault: {:<12} {} (held-out NMSE {:.4} with a normal sensor, {:.4} corrected)",
            f.channel, f.correction, f.nmse_uncorrected, f.nmse_corrected
        );
    }
    for q in &v.data_quality {
        let ranges: Vec<String> = q
            .ranges
            .iter()
            .take(3)
            .map(|r| format!("{:.2}–{:.2} s", r[0], r[1]))
            .collect();
        let _ = writeln!(
            s,
            "  data quality: {:<12} {:?} on {}, {:.2} % of it ({}{}), {:?}: {}",
            q.channel,
            q.problem,
            q.run,
            100.0 * q.fraction,
            ranges.join(", "),
            if q.ranges.len() > 3 { ", …" } else { "" },
            q.action,
            q.detail
        );
    }
    if let Some(rd) = &v.run_dependent {
        let _ = writeln!(s, "  changes between runs: {}", rd.message);
    }
    if let Some(l) = &d.logger {
        let _ = writeln!(s, "  logger's filter ({}): {}", l.source, l.description);
    }
    for r in &d.roads {
        let e = &r.estimate;
        let resolved = e.bands.iter().filter(|b| b.resolved).count();
        let _ = writeln!(
            s,
            "  road of {} estimated from the vehicle's channels: class {:?} (Gd(n0) = {:.3e} m³), {} of {} bands resolved, posterior error {:.3} mm rms, {:.1} % of the channels' variance left",
            e.run,
            e.class,
            e.gd_n0,
            resolved,
            e.bands.len(),
            1e3 * e.error_rms,
            100.0 * e.unexplained
        );
        if !e.blind_spots.is_empty() {
            let spots: Vec<String> = e
                .blind_spots
                .iter()
                .map(|(a, b)| format!("{a:.2}–{b:.2} m"))
                .collect();
            let _ = writeln!(
                s,
                "    wavelengths the layout cannot resolve: {}",
                spots.join(", ")
            );
        }
        if let Some(c) = &r.against_measured {
            let _ = writeln!(
                s,
                "    its measured road against it: gain {:.3}, delay {:+.1} ms, offset {:+.2} mm, {:.3} mm rms more ({:.0} %){}",
                c.gain,
                1e3 * c.delay,
                1e3 * c.offset,
                1e3 * c.extra_noise,
                100.0 * c.extra_share,
                c.finding
                    .as_deref()
                    .map(|f| format!(" — data quality: {f}"))
                    .unwrap_or_default()
            );
        }
    }
    for i in &d.inputs {
        if let Some(e) = &i.road_error {
            let _ = writeln!(
                s,
                "  road channel of {}: an error of {:.3} mm rms found in its spectrum (noise and folded texture; the road's waviness {:.2}): the model drove over its Wiener estimate",
                i.run,
                1e3 * e.rms,
                e.waviness
            );
        }
    }
    let _ = writeln!(
        s,
        "  noise floors and residual tests (held-out run, NMSE units):"
    );
    let _ = writeln!(
        s,
        "    channel        floor  source       incoherent  texture  residual tests"
    );
    for r in &v.residual_tests {
        let _ = writeln!(
            s,
            "    {:<12} {:.5}  {:<12} {:.5}     {:.5}  {}",
            r.channel,
            r.floor,
            format!("{:?}", r.floor_source).to_lowercase(),
            r.floor_incoherent,
            r.floor_texture,
            if r.passed { "passed" } else { "FAILED" }
        );
    }
    let _ = writeln!(s, "  sensors (kept apart from the physics):");
    for x in &d.sensors {
        let _ = writeln!(
            s,
            "    {:<12} delay {:>7.2} ms (±{:.2})  gain {:+.3} (±{:.3}){}  drift {:+.2e}/s{}",
            x.channel,
            1e3 * x.delay,
            0.5e3 * (x.delay_interval[1] - x.delay_interval[0]),
            x.gain,
            0.5 * (x.gain_interval[1] - x.gain_interval[0]),
            if x.gain_at_bound { " [at a bound]" } else { "" },
            x.drift,
            if x.delay_at_bound {
                "  [delay at the edge of its search]"
            } else {
                ""
            }
        );
    }
    let sh = &d.shrink;
    let _ = writeln!(
        s,
        "\n3. How far it shrinks (held-out): nominal {:.5} → recalibrated {:.5} → chosen {:.5} ({:+.1} %)",
        sh.nominal_cost,
        sh.null_cost,
        sh.chosen_cost,
        -100.0 * sh.total_fraction
    );
    for c in &sh.channels {
        let _ = writeln!(
            s,
            "  {:<12} NRMSE {:.3} → {:.3} ({:+.1} %)",
            c.channel, c.before, c.after, c.change_percent
        );
    }
    let _ = writeln!(
        s,
        "  parameters of the chosen model (recalibration as factors):"
    );
    let _ = writeln!(
        s,
        "    {:<34} {:>12} {:>27} unit",
        "",
        "value",
        format!("{:.0} % interval", 100.0 * d.level),
    );
    for p in &d.params {
        let _ = writeln!(
            s,
            "    {:<34} {:>12.5e} [{:>12.5e}, {:>12.5e}] {}{}",
            p.key,
            p.value,
            p.interval[0],
            p.interval[1],
            p.unit,
            match (p.identified, p.at_bound) {
                (true, _) => "",
                (false, true) => "  [at a bound: not identified]",
                (false, false) => "  [not identified: the interval spans half its range]",
            }
        );
    }
    for x in d.drift.iter().filter(|x| x.drifted) {
        let _ = writeln!(
            s,
            "    drift: {} is {:.4e} on the fit run, {:.4e} held out ({:.1} σ)",
            x.key, x.fit, x.holdout, x.z
        );
    }
    if !d.limits.is_empty() {
        let _ = writeln!(
            s,
            "  limited speeds of the chosen model (band over draws of its values):"
        );
        for b in &d.limits {
            let _ = writeln!(s, "    {}", b.sentence(&d.options.limits.speeds));
        }
    }
    if d.runs.len() > 2 {
        let _ = writeln!(
            s,
            "\n4. Per run (cost: nominal → recalibrated → chosen; gain of the chosen){}",
            if d.holds_on_every_run {
                ", the verdict holds on every held-out run"
            } else {
                ", the verdict does NOT hold on every held-out run"
            }
        );
        for r in &d.runs {
            let _ = writeln!(
                s,
                "  {:<28} {:<8} {:.4} → {:.4} → {:.4}  {:>+6.1} %{}",
                r.run,
                r.role,
                r.nominal_cost,
                r.null_cost,
                r.chosen_cost,
                100.0 * r.gain,
                match r.holds {
                    Some(true) => "  holds",
                    Some(false) => "  does not hold",
                    None => "",
                }
            );
        }
    }
    s
}

/// The report's index page and its figures in `dir`: the gap map, the PSDs, the
/// residual in time, the candidates, the weights and intervals, the fingerprint, and
/// the next test's ranking when one was planned.
fn write_report(dir: &Path, d: &Diagnosis, next: Option<&NextTest>) -> Result<PathBuf> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating report directory {}", dir.display()))?;
    let put = |name: &str, text: &str| -> Result<()> {
        frw_io::atomic::write_atomic(&dir.join(name), |w| w.write_all(text.as_bytes()))?;
        Ok(())
    };
    let g = &d.gap_holdout;
    let rows: Vec<String> = g.channels.iter().map(|c| c.channel.clone()).collect();
    let cols: Vec<String> = g
        .band_centers
        .iter()
        .map(|c| frw_core::spectra::nominal_center(*c).to_string())
        .collect();
    let nb = cols.len();
    let values: Vec<Vec<f64>> = g
        .bands
        .chunks(nb.max(1))
        .map(|r| r.iter().map(|b| b.residual).collect())
        .collect();
    put(
        "gap_map.svg",
        &heatmap(
            "Gap map: nominal model, held-out run (channel × 1/3-octave band, Hz)",
            &rows,
            &cols,
            &values,
        ),
    )?;
    let mut md = String::from("# frw diagnose\n\n![gap map](gap_map.svg)\n\n```text\n");
    md.push_str(&summary(d));
    md.push_str("```\n\n## PSDs: measured, nominal, corrected (held-out run)\n\n");
    for sp in &d.spectra {
        let unit = frw_core::channels::unit(&sp.channel);
        let name = format!("psd_{}.svg", sp.channel);
        put(
            &name,
            &svg(
                &Frame {
                    title: format!("{} PSD, held-out run", sp.channel),
                    xlabel: "f (Hz)".into(),
                    ylabel: format!("PSD ({unit}²/Hz)"),
                    logx: true,
                    logy: true,
                },
                &[
                    Series {
                        label: "measured".into(),
                        x: &sp.f,
                        y: &sp.measured,
                    },
                    Series {
                        label: "nominal".into(),
                        x: &sp.f,
                        y: &sp.nominal,
                    },
                    Series {
                        label: "corrected".into(),
                        x: &sp.f,
                        y: &sp.corrected,
                    },
                ],
            ),
        )?;
        let _ = writeln!(md, "![{0}]({name})\n", sp.channel);
    }
    let t: Vec<f64> = (0..g.energy_per_second.len())
        .map(|k| g.energy_start + k as f64 + 0.5)
        .collect();
    put(
        "windows.svg",
        &svg(
            &Frame {
                title: "Residual energy per second over its mean (nominal, held-out); flagged windows exceed 2".into(),
                xlabel: "t (s)".into(),
                ylabel: "energy / mean".into(),
                logx: false,
                logy: false,
            },
            &[Series { label: "nominal".into(), x: &t, y: &g.energy_per_second }],
        ),
    )?;
    md.push_str("## Time: where the residual concentrates\n\n![windows](windows.svg)\n\n");
    let labels: Vec<String> = d.candidates.iter().map(|c| c.name.clone()).collect();
    let gains: Vec<f64> = d.candidates.iter().map(|c| c.gain).collect();
    put(
        "candidates.svg",
        &bars(
            "Held-out gain of each candidate over the structure it extends",
            "gain (1 − score / base score)",
            &labels,
            &gains,
        ),
    )?;
    let hyps: Vec<String> = d
        .verdict
        .weights
        .iter()
        .map(|w| w.hypothesis.clone())
        .collect();
    let weights: Vec<f64> = d.verdict.weights.iter().map(|w| w.weight).collect();
    put(
        "weights.svg",
        &bars(
            "Weight of each hypothesis: share of held-out bootstrap resamples that select it",
            "weight",
            &hyps,
            &weights,
        ),
    )?;
    let keys: Vec<String> = d
        .params
        .iter()
        .map(|p| format!("{} ({})", p.key, p.unit))
        .collect();
    let spans: Vec<(f64, f64)> = d
        .params
        .iter()
        .map(|p| {
            let v = p.value.abs().max(1e-300);
            ((p.interval[0] - p.value) / v, (p.interval[1] - p.value) / v)
        })
        .collect();
    let identified: Vec<bool> = d.params.iter().map(|p| p.identified).collect();
    put(
        "intervals.svg",
        &intervals(
            &format!(
                "{:.0} % intervals of the chosen model's values",
                100.0 * d.level
            ),
            &keys,
            &spans,
            &identified,
        ),
    )?;
    md.push_str(
        "## Candidates\n\n![candidates](candidates.svg)\n\n## How sure\n\n![weights](weights.svg)\n\n![intervals](intervals.svg)\n\n## Fingerprint of the chosen model\n\n",
    );
    md.push_str("Gap concentration (×) under each state condition, recalibration only → chosen model:\n\n| condition | before | after |\n|---|---|---|\n");
    for (n, a, b) in &d.fingerprint.conditions {
        let _ = writeln!(md, "| {n} | {a:.2} | {b:.2} |");
    }
    let before: Vec<Vec<f64>> = d
        .fingerprint
        .bands
        .chunks(nb.max(1))
        .map(|r| r.iter().map(|b| b.2).collect())
        .collect();
    let after: Vec<Vec<f64>> = d
        .fingerprint
        .bands
        .chunks(nb.max(1))
        .map(|r| r.iter().map(|b| b.3).collect())
        .collect();
    put(
        "fingerprint_before.svg",
        &heatmap(
            "Residual, recalibration only (held-out)",
            &rows,
            &cols,
            &before,
        ),
    )?;
    put(
        "fingerprint_after.svg",
        &heatmap("Residual, chosen model (held-out)", &rows, &cols, &after),
    )?;
    md.push_str("\n![before](fingerprint_before.svg)\n\n![after](fingerprint_after.svg)\n");
    if let Some(nt) = next {
        let labels: Vec<String> = nt
            .ranking
            .iter()
            .map(|r| {
                format!(
                    "{:?} {:.0} m/s{}{}{}",
                    r.class,
                    r.speed,
                    r.obstacle
                        .map_or(String::new(), |h| format!(" {h:.2} m obstacle")),
                    if r.added.is_empty() { "" } else { " +channels" },
                    match &r.rehearsal {
                        Some(h) if h.settled => " (settles)",
                        Some(_) => " (does not settle)",
                        None => "",
                    }
                )
            })
            .collect();
        let seps: Vec<f64> = nt
            .ranking
            .iter()
            .map(|r| (1.0 + r.separation).log10())
            .collect();
        put(
            "next_test.svg",
            &bars(
                "Next test: how far each candidate sets the leading hypotheses apart (first: recommended)",
                "log10(1 + separation)",
                &labels,
                &seps,
            ),
        )?;
        md.push_str("\n## The next test\n\n![next test](next_test.svg)\n\n```text");
        md.push_str(&next_test_table(nt));
        md.push_str("```\n");
    }
    let index = dir.join("index.md");
    put("index.md", &md)?;
    Ok(index)
}
