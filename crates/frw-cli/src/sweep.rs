//! `frw sweep`: a grid of runs in parallel (rayon over all cores), with a progress bar, a
//! results table (CSV and JSON, one row per run) and the ride-limited speed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use frw_io::sweep::{Crossing, PointResult, Sweep, crossing};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Value, json};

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

fn as_f64(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// One ride-limited speed: the non-speed coordinates, the limit, and the speed (m/s).
struct Limit {
    group: BTreeMap<String, toml::Value>,
    limit: f64,
    speed: Crossing,
}

fn ride_limits(sweep: &Sweep, rows: &[PointResult]) -> Vec<Limit> {
    let Some(rl) = &sweep.ride_limit else {
        return vec![];
    };
    // group key -> (its coordinates, (speed, a_w) points)
    type Group = (BTreeMap<String, toml::Value>, Vec<(f64, f64)>);
    let mut groups: BTreeMap<String, Group> = BTreeMap::new();
    for r in rows {
        let mut g = r.coordinates.clone();
        let speed = g
            .remove("run.speed")
            .as_ref()
            .and_then(as_f64)
            .unwrap_or(f64::NAN);
        let a_w = if rl.position == "cg" {
            r.comfort_cg.a_w
        } else {
            r.comfort_seat.a_w
        };
        let key = format!("{g:?}");
        groups
            .entry(key)
            .or_insert_with(|| (g, vec![]))
            .1
            .push((speed, a_w));
    }
    let mut out = vec![];
    for (_, (g, mut pts)) in groups {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (s, a): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
        for &limit in &rl.a_w {
            out.push(Limit {
                group: g.clone(),
                limit,
                speed: crossing(&s, &a, limit),
            });
        }
    }
    out
}

fn crossing_text(c: Crossing) -> String {
    match c {
        Crossing::At(s) => format!("{s:.2} m/s"),
        Crossing::BelowRange => "below the slowest swept speed".into(),
        Crossing::NotReached => "not reached at the fastest swept speed".into(),
    }
}

fn write_csv(path: &Path, sweep: &Sweep, rows: &[PointResult]) -> Result<()> {
    frw_io::atomic::write_atomic(path, |w| {
        let mut header: Vec<String> = vec!["index".into()];
        header.extend(sweep.axes.iter().map(|a| a.key.clone()));
        if let Some(r) = rows.first() {
            header.extend(
                r.stats
                    .iter()
                    .flat_map(|s| [format!("{}.max", s.name), format!("{}.rms", s.name)]),
            );
        }
        header.extend(
            [
                "cg.a_w",
                "cg.vdv",
                "cg.mtvv",
                "seat.a_w",
                "seat.vdv",
                "seat.mtvv",
            ]
            .map(String::from),
        );
        writeln!(w, "{}", header.join(","))?;
        for r in rows {
            let mut line = vec![r.index.to_string()];
            line.extend(sweep.axes.iter().map(|a| cell(&r.coordinates[&a.key])));
            line.extend(
                r.stats
                    .iter()
                    .flat_map(|s| [s.max_abs.to_string(), s.rms.to_string()]),
            );
            for c in [&r.comfort_cg, &r.comfort_seat] {
                line.extend([c.a_w, c.vdv, c.mtvv].map(|v| v.to_string()));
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
    rows: &[PointResult],
    limits: &[Limit],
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
        e.1.push(if position == "cg" {
            r.comfort_cg.a_w
        } else {
            r.comfort_seat.a_w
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
            .axes
            .iter()
            .map(|a| a.key.as_str())
            .collect::<Vec<_>>()
            .join(" × ")
    );
    if !limits.is_empty() {
        md.push_str(
            "## Ride-limited speed\n\n| group | a_w limit (m/s²) | speed (m/s) |\n|---|---|---|\n",
        );
        for l in limits {
            let g = group_label(&l.group);
            md.push_str(&format!(
                "| {g} | {} | {} |\n",
                l.limit,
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
    let n = sweep.len();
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
    let rows: Vec<PointResult> = pool.install(|| {
        (0..n)
            .into_par_iter()
            .map(|i| {
                let r = sweep.run_point(i);
                bar.inc(1);
                r
            })
            .collect::<std::result::Result<Vec<_>, _>>()
    })?;
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let limits = ride_limits(&sweep, &rows);
    if let Some(p) = &output {
        write_csv(p, &sweep, &rows)?;
    }
    let index = report
        .as_deref()
        .map(|d| write_report(d, &sweep, &rows, &limits))
        .transpose()?;
    if json_out {
        let rows_json: Vec<Value> = rows
            .iter()
            .map(|r| {
                json!({
                    "index": r.index,
                    "coordinates": r.coordinates,
                    "metrics": frw_core::metrics::by_name(&r.stats),
                    "comfort": {"cg": r.comfort_cg, "seat": r.comfort_seat},
                })
            })
            .collect();
        let limits_json: Vec<Value> = limits
            .iter()
            .map(|l| json!({"group": l.group, "a_w_limit": l.limit, "speed": l.speed}))
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "sweep": path, "points": n, "threads": pool.current_num_threads(), "elapsed_s": elapsed,
                "axes": sweep.axes, "rows": rows_json, "ride_limit": limits_json, "output": output, "report": index,
            }))?
        );
    } else {
        println!(
            "{}: {n} runs on {} threads in {elapsed:.2} s",
            path.display(),
            pool.current_num_threads()
        );
        let keys: Vec<&str> = sweep.axes.iter().map(|a| a.key.as_str()).collect();
        println!(
            "  {}  {:>10} {:>10} {:>10}",
            keys.iter().map(|k| format!("{k:>14}")).collect::<String>(),
            "BA RMS",
            "a_w cg",
            "a_w seat"
        );
        for r in &rows {
            let ba = r
                .stats
                .iter()
                .find(|s| s.name == "body_acc")
                .map_or(f64::NAN, |s| s.rms);
            println!(
                "  {}  {:>10.4} {:>10.4} {:>10.4}",
                keys.iter()
                    .map(|k| format!("{:>14}", cell(&r.coordinates[*k])))
                    .collect::<String>(),
                ba,
                r.comfort_cg.a_w,
                r.comfort_seat.a_w
            );
        }
        if !limits.is_empty() {
            println!(
                "\nride-limited speed (a_w at the {}):",
                sweep
                    .ride_limit
                    .as_ref()
                    .map_or("seat", |r| r.position.as_str())
            );
            for l in &limits {
                let g = group_label(&l.group);
                println!(
                    "  {g:<30} a_w = {:<6} m/s^2: {}",
                    l.limit,
                    crossing_text(l.speed)
                );
            }
        }
        if let Some(p) = &output {
            println!("results: {}", p.display());
        }
        if let Some(p) = &index {
            println!("report: {}", p.display());
        }
    }
    Ok(())
}
