//! `frw sweep`: a grid of runs in parallel (rayon over all cores), with a progress bar, a
//! results table (CSV and JSON, one row per run) and the ride- and shock-limited speeds
//! (computed by [`Sweep::limits`]; rendered here).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use frw_io::ops::stats_in_order;
use frw_io::sweep::{Crossing, LimitRow, Sweep, SweepReport, SweepRow, as_f64};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::plot::{Frame, Series, svg};

fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// "key=value key=value" of the non-speed coordinates of a group.
fn group_label(g: &BTreeMap<String, toml::Value>) -> String {
    g.iter()
        .map(|(k, v)| format!("{k}={}", cell(v)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// "a_w at the seat", "absorbed power at the seat", "shock, half_round 0.203 m at 20 m".
fn limit_label(l: &LimitRow) -> String {
    match &l.obstacle {
        Some(o) => format!("shock, {} {:.3} m at {} m", o.shape, o.size, o.at),
        None => format!("{} at the {}", l.criterion.replace('_', " "), l.position),
    }
}

fn crossing_text(c: Crossing) -> String {
    match c {
        Crossing::At(s) => format!("{s:.2} m/s"),
        Crossing::BelowRange => "below the slowest swept speed".into(),
        Crossing::NotReached => "not reached at the fastest swept speed".into(),
    }
}

fn write_csv(path: &Path, sweep: &Sweep, rows: &[SweepRow]) -> Result<()> {
    frw_io::atomic::write_atomic(path, |w| {
        let mut header: Vec<String> = vec!["index".into()];
        header.extend(sweep.grid.axes.iter().map(|a| a.key.clone()));
        if let Some(r) = rows.first() {
            header.extend(
                stats_in_order(&r.figures.metrics)
                    .iter()
                    .flat_map(|s| [format!("{}.max", s.name), format!("{}.rms", s.name)]),
            );
        }
        header.extend(
            [
                "cg.a_w",
                "cg.vdv",
                "cg.mtvv",
                "cg.absorbed_power",
                "seat.a_w",
                "seat.vdv",
                "seat.mtvv",
                "seat.absorbed_power",
            ]
            .map(String::from),
        );
        writeln!(w, "{}", header.join(","))?;
        for r in rows {
            let mut line = vec![r.index.to_string()];
            line.extend(sweep.grid.axes.iter().map(|a| cell(&r.coordinates[&a.key])));
            line.extend(
                stats_in_order(&r.figures.metrics)
                    .iter()
                    .flat_map(|s| [s.max_abs.to_string(), s.rms.to_string()]),
            );
            let c = &r.figures.comfort;
            for c in [&c.cg, &c.seat] {
                line.extend([c.a_w, c.vdv, c.mtvv, c.absorbed_power].map(|v| v.to_string()));
            }
            writeln!(w, "{}", line.join(","))?;
        }
        Ok(())
    })?;
    Ok(())
}

fn write_report(
    dir: &Path,
    sweep: &Sweep,
    rows: &[SweepRow],
    limits: &[LimitRow],
) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let position = sweep
        .ride_limit
        .as_ref()
        .map_or("seat", |r| r.position.as_str());
    let mut groups: BTreeMap<String, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for r in rows {
        let mut g = r.coordinates.clone();
        let Some(speed) = g.remove("run.speed").as_ref().and_then(as_f64) else {
            continue;
        };
        let label = group_label(&g);
        let e = groups
            .entry(if label.is_empty() {
                "a_w".into()
            } else {
                label
            })
            .or_default();
        e.0.push(speed);
        let c = &r.figures.comfort;
        e.1.push(if position == "cg" {
            c.cg.a_w
        } else {
            c.seat.a_w
        });
    }
    for (s, a) in groups.values_mut() {
        let mut idx: Vec<usize> = (0..s.len()).collect();
        idx.sort_by(|&i, &j| s[i].total_cmp(&s[j]));
        (*s, *a) = (
            idx.iter().map(|&i| s[i]).collect(),
            idx.iter().map(|&i| a[i]).collect(),
        );
    }
    let series: Vec<Series> = groups
        .iter()
        .map(|(l, (s, a))| Series {
            label: l.clone(),
            x: s,
            y: a,
        })
        .collect();
    let frame = Frame {
        title: format!("ISO 2631-1 a_w at the {position} against speed"),
        xlabel: "speed (m/s)".into(),
        ylabel: "a_w (m/s^2)".into(),
        logx: false,
        logy: false,
    };
    frw_io::atomic::write_atomic(&dir.join("a_w_vs_speed.svg"), |w| {
        w.write_all(svg(&frame, &series).as_bytes())
    })?;
    let mut md = format!(
        "# frw sweep: {}\n\n{} runs over {}\n\n![a_w against speed](a_w_vs_speed.svg)\n\n",
        sweep.path.display(),
        rows.len(),
        sweep
            .grid
            .axes
            .iter()
            .map(|a| a.key.as_str())
            .collect::<Vec<_>>()
            .join(" × ")
    );
    for (criterion, file, title, unit) in [
        (
            "absorbed_power",
            "absorbed_power_vs_speed.svg",
            "absorbed power",
            "W",
        ),
        ("shock", "shock_vs_speed.svg", "shock peak at the seat", "g"),
    ] {
        let rows: Vec<&LimitRow> = limits.iter().filter(|l| l.criterion == criterion).collect();
        if rows.is_empty() {
            continue;
        }
        let lo = rows
            .iter()
            .flat_map(|l| l.speeds.first())
            .fold(f64::INFINITY, |a, &b| a.min(b));
        let hi = rows
            .iter()
            .flat_map(|l| l.speeds.last())
            .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
        let line = [lo, hi];
        let level = [rows[0].limit; 2];
        let mut series: Vec<Series> = rows
            .iter()
            .map(|l| Series {
                label: limit_label(l),
                x: &l.speeds,
                y: &l.values,
            })
            .collect();
        series.push(Series {
            label: format!("limit {} {unit}", rows[0].limit),
            x: &line,
            y: &level,
        });
        let frame = Frame {
            title: format!("{title} against speed"),
            xlabel: "speed (m/s)".into(),
            ylabel: format!("{title} ({unit})"),
            logx: false,
            logy: false,
        };
        frw_io::atomic::write_atomic(&dir.join(file), |w| {
            w.write_all(svg(&frame, &series).as_bytes())
        })?;
        md.push_str(&format!("![{title} against speed]({file})\n\n"));
    }
    if !limits.is_empty() {
        md.push_str(
            "## Limited speeds\n\n| group | criterion | limit | speed (m/s) |\n|---|---|---|---|\n",
        );
        for l in limits {
            md.push_str(&format!(
                "| {} | {} | {} {} | {} |\n",
                group_label(&l.group),
                limit_label(l),
                l.limit,
                l.unit,
                crossing_text(l.speed)
            ));
        }
    }
    let index = dir.join("index.md");
    frw_io::atomic::write_atomic(&index, |w| w.write_all(md.as_bytes()))?;
    Ok(index)
}

pub fn run(
    path: &Path,
    output: Option<PathBuf>,
    report: Option<PathBuf>,
    threads: Option<usize>,
    json_out: bool,
) -> Result<()> {
    let sweep = Sweep::load(path)?;
    let n = sweep.grid.len();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("starting the thread pool")?;
    let bar = ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("sweep [{bar:40}] {pos}/{len} runs, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let start = Instant::now();
    let rows: Vec<SweepRow> = pool.install(|| {
        (0..n)
            .into_par_iter()
            .map(|i| {
                let r = sweep.grid.run_point(i);
                bar.inc(1);
                r
            })
            .collect::<std::result::Result<Vec<_>, _>>()
    })?;
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let limits = sweep.limits(&rows)?;
    if let Some(p) = &output {
        write_csv(p, &sweep, &rows)?;
    }
    let index = report
        .as_deref()
        .map(|d| write_report(d, &sweep, &rows, &limits))
        .transpose()?;
    let r = SweepReport {
        sweep: path.to_path_buf(),
        points: n,
        threads: pool.current_num_threads(),
        elapsed_s: elapsed,
        axes: sweep.grid.axes.clone(),
        rows,
        limits,
        output,
        report: index,
    };
    if json_out {
        return crate::commands::print_json(&r);
    }
    println!(
        "{}: {n} runs on {} threads in {elapsed:.2} s",
        path.display(),
        r.threads
    );
    let keys: Vec<&str> = r.axes.iter().map(|a| a.key.as_str()).collect();
    println!(
        "  {}  {:>10} {:>10} {:>10}",
        keys.iter().map(|k| format!("{k:>14}")).collect::<String>(),
        "BA RMS",
        "a_w cg",
        "a_w seat"
    );
    for row in &r.rows {
        let ba = row
            .figures
            .metrics
            .get("body_acc")
            .map_or(f64::NAN, |s| s.rms);
        println!(
            "  {}  {:>10.4} {:>10.4} {:>10.4}",
            keys.iter()
                .map(|k| format!("{:>14}", cell(&row.coordinates[*k])))
                .collect::<String>(),
            ba,
            row.figures.comfort.cg.a_w,
            row.figures.comfort.seat.a_w
        );
    }
    if !r.limits.is_empty() {
        println!("\nlimited speeds:");
        for l in &r.limits {
            println!(
                "  {:<30} {:<34} {:>6} {:<5}: {}",
                group_label(&l.group),
                limit_label(l),
                l.limit,
                l.unit,
                crossing_text(l.speed)
            );
        }
    }
    if let Some(p) = &r.output {
        println!("results: {}", p.display());
    }
    if let Some(p) = &r.report {
        println!("report: {}", p.display());
    }
    Ok(())
}
